<scene version="3.0.0">
    <shape type="sphere">
        <point name="center" x="1" y="2"/>
    </shape>
</scene>
