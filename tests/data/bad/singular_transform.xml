<scene version="3.0.0">
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1, 0, 1"/>
        </transform>
    </shape>
</scene>
