<scene version="3.0.0">
    <shape type="rectangle">
        <transform name="to_world">
            <translate x="1">
                <scale value="2"/>
            </translate>
        </transform>
    </shape>
</scene>
